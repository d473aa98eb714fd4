    <root BTCPP_format="4">
       <BehaviorTree>
          <ForceSuccess>
            <AlwaysSuccess/>
          </ForceSuccess>
       </BehaviorTree>
    </root>
